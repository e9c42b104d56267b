<scene version="3.0.0">
    <texture type="bitmap" id="tex">
        <string name="filename" value="../scenes/assets/checker.png"/>
    </texture>
    <shape type="rectangle">
        <ref id="tex"/>
    </shape>
</scene>
