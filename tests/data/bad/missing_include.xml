<scene version="3.0.0">

    <include filename="fragments/not_there.xml"/>
</scene>
